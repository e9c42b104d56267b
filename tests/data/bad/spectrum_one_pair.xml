<scene version="3.0.0">
    <bsdf type="diffuse" id="red">
        <spectrum name="reflectance" value="500:0.5"/>
    </bsdf>
</scene>
