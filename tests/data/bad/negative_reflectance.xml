<scene version="3.0.0">
    <bsdf type="diffuse">
        <rgb name="reflectance" value="-1, 0.5, 0.5"/>
    </bsdf>
</scene>
