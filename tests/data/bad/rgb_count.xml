<scene version="3.0.0">
    <bsdf type="diffuse">
        <rgb name="reflectance" value="0.1, 0.2"/>
    </bsdf>
</scene>
